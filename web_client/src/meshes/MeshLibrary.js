// The Meshes section: the meshes stored on the server, uploads, and which mesh is A and which B.
// A chosen mesh is loaded into its viewport; then the library emits
//   'shown' ( side, record )  — mesh `record` is now side `side` (a new choice or an upload)
// App wires that to the net editor (whose chain previews and decomposition belong to the old mesh).
// Before a person replaces a shown mesh (a select or an upload) it asks `confirmChange( side )`:
// false keeps the old mesh (App asks whether to drop the feature net there).

import { Emitter } from '../app/Emitter.js';
import { $, guarded } from '../app/dom.js';

export const SIDES = [ 'a', 'b' ];

export class MeshLibrary extends Emitter {

	/**
	 * @param api            the ApiClient
	 * @param geometryLoader turns GET /meshes/{id}/geometry bytes into a SurfaceMesh
	 * @param views          { a, b }: the two Viewports
	 * @param report         { info( text ), warn( text ), error( e ) }: messages on the page
	 */
	constructor( { api, geometryLoader, views, report, confirmChange = () => true } ) {

		super();
		this.api = api;
		this.geometryLoader = geometryLoader;
		this.views = views;
		this.report = report;
		this.confirmChange = confirmChange;
		this.meshes = []; // records from GET /meshes
		this.selected = { a: null, b: null }; // records of the meshes shown as A and B
		this._emptyNote = null; // "no stored meshes" note, removed by the first upload

	}

	/** Id of the mesh chosen for `side`, or null. */
	meshId( side ) {

		return this.selected[ side ] ? this.selected[ side ].id : null;

	}

	bothChosen() {

		return !! ( this.selected.a && this.selected.b );

	}

	/**
	 * Lists the stored meshes and shows `keep` ({ a, b } ids of the last session) when they are
	 * still stored, else the two newest as A and B.
	 */
	async showStored( keep = null ) {

		await this.refresh();
		const stored = ( id ) => id && this.meshes.some( ( m ) => m.id === id );
		if ( keep && ( stored( keep.a ) || stored( keep.b ) ) ) {

			await Promise.all( [ 'a', 'b' ].filter( ( s ) => stored( keep[ s ] ) ).map( ( s ) => this.select( s, keep[ s ] ) ) );

		} else if ( this.meshes.length >= 2 ) {

			// Newest first: show the two newest as A and B.
			await Promise.all( [ this.select( 'a', this.meshes[ 1 ].id ), this.select( 'b', this.meshes[ 0 ].id ) ] );

		} else if ( this.meshes.length === 1 ) {

			await this.select( 'a', this.meshes[ 0 ].id );

		} else {

			this._emptyNote = this.report.info( 'No stored meshes yet: upload A and B.' );

		}

	}

	async refresh() {

		this.meshes = await this.api.listMeshes();
		for ( const side of SIDES ) {

			const sel = $( 'mesh-' + side );
			const current = this.meshId( side ) || '';
			sel.textContent = '';
			const none = document.createElement( 'option' );
			none.value = '';
			none.textContent = '— choose —';
			sel.appendChild( none );
			for ( const m of this.meshes ) {

				const o = document.createElement( 'option' );
				o.value = m.id;
				o.textContent = m.name + ' (' + m.vertices + ' v, ' + m.faces + ' f)';
				sel.appendChild( o );

			}

			sel.value = current;

		}

	}

	async upload( side, file ) {

		if ( this._emptyNote ) this._emptyNote.remove();
		const note = this.report.info( 'Uploading ' + file.name + '…', 'mesh' );
		let record;
		try {

			record = await this.api.uploadMesh( await file.arrayBuffer(), file.name );

		} catch ( e ) {

			note.remove();
			// Name the file: the server's message only says what is wrong with its bytes.
			const why = String( e.message || e ).replace( /^ApiClient: /, '' );
			e.message = 'Upload of ' + file.name + ' failed: ' + ( why.startsWith( file.name + ': ' ) ? why.slice( file.name.length + 2 ) : why );
			throw e;

		}

		await this.refresh();
		await this.select( side, record.id );
		// The same note says how it went, so uploads do not pile up messages.
		note.textContent = 'Uploaded ' + file.name + ' as ' + side.toUpperCase() + ': ' + record.vertices + ' vertices, ' + record.faces + ' faces, genus ' + record.genus;
		return record;

	}

	/** Loads mesh `id` into the viewport of `side`; emits 'shown'. */
	async select( side, id ) {

		const view = this.views[ side ];
		if ( ! id ) return;
		const record = this.meshes.find( ( m ) => m.id === id ) || await this.api.getMesh( id );
		$( 'info-' + side ).textContent = 'loading ' + record.name + '…';
		const surface = await this.geometryLoader.parseAsync( await this.api.getGeometry( id ) );
		if ( surface.vertexCount !== record.vertices ) {

			this.report.warn( 'Mesh ' + record.name + ': the geometry has ' + surface.vertexCount + ' vertices, the record says ' + record.vertices );

		}

		this.selected[ side ] = record;
		$( 'mesh-' + side ).value = id;
		view.setSurface( surface );
		$( 'info-' + side ).textContent = record.name + ' · ' + record.vertices + ' vertices · ' + record.faces + ' faces · genus ' + record.genus;
		if ( this.bothChosen() ) this.setLinkCameras( $( 'link-cameras' ).checked );
		this.emit( 'shown', side, record );
		return record;

	}

	setLinkCameras( on ) {

		this.views.a.setLinkEnabled( on );
		return this;

	}

	/** Listens to the mesh selects, the upload inputs and the link-cameras box. */
	bindControls() {

		const guard = guarded( ( e ) => this.report.error( e ) );
		for ( const side of SIDES ) {

			$( 'mesh-' + side ).addEventListener( 'change', guard( async ( e ) => {

				const id = e.target.value;
				if ( ! id || id === this.meshId( side ) ) return;
				if ( ! await this.confirmChange( side ) ) {

					e.target.value = this.meshId( side ) || '';
					return;

				}

				await this.select( side, id );

			} ) );
			$( 'upload-' + side ).addEventListener( 'change', guard( async ( e ) => {

				const file = e.target.files[ 0 ];
				e.target.value = '';
				if ( ! file ) return;
				if ( ! await this.confirmChange( side ) ) return;
				await this.upload( side, file );

			} ) );

		}

		$( 'link-cameras' ).addEventListener( 'change', ( e ) => this.setLinkCameras( e.target.checked ) );
		return this;

	}

}
