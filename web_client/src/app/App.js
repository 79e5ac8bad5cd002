// The page: wires the API, the three viewports, the feature net and the morph playback together.
// Exposed as window.polymorph for the end-to-end tests.

import { Vector3 } from 'three';
import { ApiClient, ApiError } from '../api/ApiClient.js';
import { JobStream } from '../stream/JobStream.js';
import { StreamFrameParser, FRAME_KIND_DRACO_PATCH } from '../stream/StreamFrameParser.js';
import { DracoWorkerDecoder } from '../draco/DracoWorkerDecoder.js';
import { FeatureFileBuilder } from '../features/FeatureFileBuilder.js';
import { PickSession } from '../features/PickSession.js';
import { parseEasing } from '../morph/bezier.js';
import { MorphPatches, PAYLOAD_DECODE_REQUEST, splitPayloadByPatch } from '../morph/MorphPatches.js';
import { Playback } from '../morph/Playback.js';
import { TangentHandles } from '../morph/TangentHandles.js';
import { GeometryLoader } from '../view/GeometryLoader.js';
import { patchColor } from '../view/SurfaceMesh.js';
import { paintPatches } from '../view/PatchPainter.js';
import { Viewport } from '../view/Viewport.js';
import { namedElements } from './namedElements.js';

const $ = ( id ) => document.getElementById( id );

export class App {

	constructor( { baseUrl = '', token = null } = {} ) {

		this.api = new ApiClient( baseUrl ).setToken( token );
		this.decoder = new DracoWorkerDecoder().setWorkerLimit( 2 );
		this.geometryLoader = new GeometryLoader().setDracoDecoder( this.decoder );
		this.net = new FeatureFileBuilder();
		this.session = new PickSession( this.net );
		this.meshes = []; // records from GET /meshes
		this.mesh = { a: null, b: null }; // selected records
		this.viewA = new Viewport( $( 'view-a' ), { name: 'a' } );
		this.viewB = new Viewport( $( 'view-b' ), { name: 'b' } );
		this.viewMorph = new Viewport( $( 'view-morph' ), { name: 'morph', background: 0x181b20 } );
		this.viewA.link( this.viewB ).setLinkEnabled( true );
		this.views = { a: this.viewA, b: this.viewB };
		this.pathCache = { a: new Map(), b: new Map() }; // "from-to" -> Promise<path>
		this.decomposition = null;
		this.highlight = { feature: - 1, patch: - 1 };
		this.job = null;
		this.stream = null;
		this.morph = new MorphPatches();
		this.viewMorph.content.add( this.morph );
		this.handles = new TangentHandles( this.viewMorph );
		this.viewMorph.overlay.add( this.handles );
		this.handles.onChange( ( feature, t ) => this.onTangentsChanged( feature, t ) );
		this.playback = new Playback();
		this.playback.onChange( ( t ) => this._showTime( t ) );
		this.consoleErrors = [];
		this.events = []; // stream events seen (for tests and debugging)
		this._lastFrameTime = performance.now();
		this._bindUi();
		this.viewA.onPick( ( p ) => this.onPick( 'a', p ) );
		this.viewB.onPick( ( p ) => this.onPick( 'b', p ) );
		requestAnimationFrame( ( t ) => this._loop( t ) );

	}

	async start() {

		try {

			await this.refreshMeshes();
			if ( this.meshes.length >= 2 ) {

				// Newest first: show the two newest as A and B.
				await Promise.all( [ this.selectMesh( 'a', this.meshes[ 1 ].id ), this.selectMesh( 'b', this.meshes[ 0 ].id ) ] );

			} else if ( this.meshes.length === 1 ) {

				await this.selectMesh( 'a', this.meshes[ 0 ].id );

			} else {

				this._emptyNote = this.info( 'No stored meshes yet: upload A and B.' );

			}

		} catch ( e ) {

			this.error( e );

		}

		return this;

	}

	// ---- meshes ---------------------------------------------------------------------------

	async refreshMeshes() {

		this.meshes = await this.api.listMeshes();
		for ( const side of [ 'a', 'b' ] ) {

			const sel = $( 'mesh-' + side );
			const current = this.mesh[ side ] ? this.mesh[ side ].id : '';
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
		const note = this.info( 'Uploading ' + file.name + '…' );
		let record;
		try {

			record = await this.api.uploadMesh( await file.arrayBuffer(), file.name );

		} catch ( e ) {

			note.remove();
			throw e;

		}

		await this.refreshMeshes();
		await this.selectMesh( side, record.id );
		// The same note says how it went, so uploads do not pile up messages.
		note.textContent = 'Uploaded ' + file.name + ' as ' + side.toUpperCase() + ': ' + record.vertices + ' vertices, ' + record.faces + ' faces, genus ' + record.genus;
		return record;

	}

	async selectMesh( side, id ) {

		const view = this.views[ side ];
		if ( ! id ) return;
		const record = this.meshes.find( ( m ) => m.id === id ) || await this.api.getMesh( id );
		$( 'info-' + side ).textContent = 'loading ' + record.name + '…';
		const surface = await this.geometryLoader.parseAsync( await this.api.getGeometry( id ) );
		if ( surface.vertexCount !== record.vertices ) {

			this.warn( 'Mesh ' + record.name + ': the geometry has ' + surface.vertexCount + ' vertices, the record says ' + record.vertices );

		}

		this.mesh[ side ] = record;
		$( 'mesh-' + side ).value = id;
		view.setSurface( surface );
		$( 'info-' + side ).textContent = record.name + ' · ' + record.vertices + ' vertices · ' + record.faces + ' faces · genus ' + record.genus;
		this.pathCache[ side ].clear();
		this.decomposition = null;
		if ( this.mesh.a && this.mesh.b ) this.setLinkCameras( $( 'link-cameras' ).checked );
		this.redrawNet();
		return record;

	}

	setLinkCameras( on ) {

		this.viewA.setLinkEnabled( on );
		return this;

	}

	// ---- picking and edits ----------------------------------------------------------------

	setMode( mode ) {

		this.session.setMode( mode );
		this.net.setCompleteNet( mode === 'pairs' );
		this.redrawNet();
		return this;

	}

	setTool( tool ) {

		this.session.setTool( tool );
		this.redrawNet();
		return this;

	}

	onPick( side, pick ) {

		try {

			const chainHit = this._chainAt( side, pick.vertexId );
			const result = this.session.pick( side, pick.vertexId, chainHit );
			this.decomposition = null;
			this.redrawNet();
			if ( result && result.message ) $( 'pick-hint' ).textContent = result.message + ' ' + this.session.hint();

		} catch ( e ) {

			this.error( e );

		}

	}

	finishChain() {

		try {

			this.session.finish();
			this.redrawNet();

		} catch ( e ) {

			this.error( e );

		}

	}

	clearNet() {

		this.net.clear();
		this.session.reset();
		this.decomposition = null;
		this.highlight = { feature: - 1, patch: - 1 };
		this.redrawNet();

	}

	saveFeatures() {

		const text = JSON.stringify( this.net.toJSON(), null, 2 );
		const a = document.createElement( 'a' );
		a.href = URL.createObjectURL( new Blob( [ text ], { type: 'application/json' } ) );
		a.download = 'features.json';
		document.body.appendChild( a );
		a.click();
		a.remove();
		setTimeout( () => URL.revokeObjectURL( a.href ), 1000 );
		return text;

	}

	loadFeatures( text ) {

		this.net.parse( text );
		// 3D points snap to the nearest vertex, as the engine does.
		for ( const f of this.net.features ) {

			if ( Array.isArray( f.a ) && this.viewA.surface ) f.a = this.viewA.surface.nearestVertex( f.a );
			if ( Array.isArray( f.b ) && this.viewB.surface ) f.b = this.viewB.surface.nearestVertex( f.b );

		}

		this.session.reset();
		this.decomposition = null;
		$( 'mode' ).querySelector( 'input[value="' + ( this.net.options.complete_net ? 'pairs' : 'single' ) + '"]' ).checked = true;
		this.session.setMode( this.net.options.complete_net ? 'pairs' : 'single' );
		this.redrawNet();
		this.info( 'Loaded ' + this.net.features.length + ' features, ' + this.net.edges().length + ' chains.' );

	}

	/** Draws features, pending picks, chain previews (or the routed chains and patches). */
	redrawNet() {

		for ( const side of [ 'a', 'b' ] ) {

			const view = this.views[ side ];
			if ( ! view.surface ) continue;
			view.clearOverlay();
			if ( this.decomposition ) {

				view.surface.colorFaces( this._facePatches( side ), ( i ) => patchColor( i ), this.highlight.patch );
				for ( const c of this.decomposition.chains ) {

					view.addPolyline( c[ 'points_' + side ], { color: c.added ? 0x99ccff : 0xff3b2f, dashed: c.added, ids: c[ 'path_' + side ], width: 3 } );

				}

			} else {

				view.surface.resetColors();
				for ( const e of this.session.allEdges() ) this._drawPreview( side, e.from, e.to );

			}

			this.net.features.forEach( ( f, i ) => {

				if ( Number.isInteger( f[ side ] ) ) {

					view.addFeatureMarker( f[ side ], String( i ), { selected: this.session.selected === i, highlight: this.highlight.feature === i } );

				}

			} );
			const pending = this.session.pending;
			if ( pending && pending.side === side ) view.addFeatureMarker( pending.vertex, '?' + pending.vertex, { selected: true } );

		}

		this._renderFeatureList();
		$( 'pick-hint' ).textContent = this.session.hint();
		$( 'finish' ).disabled = ! this.session.canFinish();

	}

	async decompose() {

		this._clearMessages();
		this.highlight = { feature: - 1, patch: - 1 };
		if ( ! this._ready() ) return null;
		try {

			const d = await this.api.decompose( this.mesh.a.id, this.mesh.b.id, this.net.toJSON() );
			this.decomposition = d;
			this.redrawNet();
			this.info( d.patches.length + ' patches (' + d.chains.length + ' chains' + ( d.chains.some( ( c ) => c.added ) ? ', ' + d.chains.filter( ( c ) => c.added ).length + ' added by completion' : '' ) + ') in ' + d.ms.toFixed( 1 ) + ' ms' );
			for ( const w of d.warnings ) this.warn( w );
			return d;

		} catch ( e ) {

			this.error( e );
			this.redrawNet();
			return null;

		}

	}

	// ---- jobs -----------------------------------------------------------------------------

	async runJob() {

		this._clearMessages();
		if ( ! this._ready() ) return null;
		this.highlight = { feature: - 1, patch: - 1 };
		if ( this.stream ) this.stream.dispose();
		this.morph.clear();
		this.handles.setFeatures( [] );
		this.playback.pause().seek( 0 );
		this._setPlaybackEnabled( false );
		this._setProgress( 0, 'submitting' );
		try {

			this.job = await this.api.submitJob( this.mesh.a.id, this.mesh.b.id, this.net.toJSON() );

		} catch ( e ) {

			this._setProgress( 0, 'failed' );
			this.error( e );
			return null;

		}

		$( 'cancel-job' ).disabled = false;
		this._setProgress( 0, this.job.state );
		this._follow( this.job.id );
		return this.job;

	}

	async cancelJob() {

		if ( ! this.job ) return;
		try {

			await this.api.cancelJob( this.job.id );
			this.info( 'Cancel requested.' );

		} catch ( e ) {

			this.error( e );

		}

	}

	_follow( jobId ) {

		const stream = new JobStream( this.api.streamUrl( jobId ) );
		stream.jobId = jobId;
		this.stream = stream;
		let framed = false;
		stream.on( 'hello', ( e ) => {

			this.events.push( e );
			this.job = e.job;

		} ).on( 'progress', ( e ) => {

			this.events.push( e );
			this._setProgress( e.job_progress !== undefined ? e.job_progress : e.progress, e.stage + ' ' + Math.round( 100 * e.progress ) + '%' );

		} ).on( 'patch', ( e ) => {

			this.events.push( e );

		} ).on( 'frame', ( frame ) => {

			if ( frame.kind !== FRAME_KIND_DRACO_PATCH ) return;
			this._addFrame( frame ).then( () => {

				if ( ! framed ) {

					framed = true;
					// First patch: look from where view A looks; done frames the whole mesh again.
					this._frameMorph( this.viewA.surface ? this.viewA.viewDirection().toArray() : null );

				}

			} );

		} ).on( 'done', async ( e ) => {

			this.events.push( e );
			this.job = e.job;
			$( 'cancel-job' ).disabled = true;
			this._setProgress( 1, 'done · decoding patches' );
			await this._pendingFrames;
			this._setProgress( 1, 'done · ' + this.morph.patches.size + ' patches' );
			this._onJobDone();

		} ).on( 'revision', ( e ) => {

			// A trajectory update: its frames came before this event and are queued.
			this.events.push( e );
			for ( const w of ( this._revisionWaiters || [] ).slice() ) if ( e.revision >= w.revision ) w.done( true );

		} ).on( 'failed', ( e ) => {

			this.events.push( e );
			this.job = e.job;
			$( 'cancel-job' ).disabled = true;
			this._setProgress( 0, 'failed' );
			this.error( new ApiError( 422, e.error.code, e.error.message, e.error.details ) );

		} ).on( 'canceled', ( e ) => {

			this.events.push( e );
			this.job = e.job;
			$( 'cancel-job' ).disabled = true;
			this._setProgress( 0, 'canceled' );
			this.info( 'Job canceled.' );

		} ).on( 'error', ( e ) => this.error( e ) );
		stream.open();

	}

	_addFrame( frame ) {

		// Decode in the worker; keep frames in order so a newer revision always lands last.
		const prev = this._pendingFrames || Promise.resolve();
		const payload = frame.payload.slice();
		this._pendingFrames = prev.then( async () => {

			try {

				const decoded = await this.decoder.decodeAsync( payload, PAYLOAD_DECODE_REQUEST );
				for ( const part of splitPayloadByPatch( decoded, frame.patch ) ) this.morph.setPatch( part.patch, frame.revision, part.decoded );
				$( 'info-morph' ).textContent = this.morph.patches.size + ' / ' + frame.patchesTotal + ' patches · ' + this.morph.vertexCount + ' vertices · ' + this.morph.faceCount + ' triangles' + ( frame.revision ? ' · revision ' + frame.revision : '' );
				this.viewMorph.requestRender();

			} catch ( e ) {

				this.error( e );

			}

		} );
		return this._pendingFrames;

	}

	/** Fits the morph view to the merged mesh at A, at B and half way, so it fills the view. */
	_frameMorph( direction = null ) {

		const s = this.morph.bounds();
		this.viewMorph.radius = s.radius;
		this.viewMorph.fitTo( this.morph.fitSets(), direction );
		this.handles.setSize( s.radius * 0.025 );

	}

	_onJobDone() {

		this._frameMorph();
		this._setPlaybackEnabled( true );
		const link = $( 'download-glb' );
		link.href = this.api.resultGlbUrl( this.job.id ) + ( this.job.revision ? '?revision=' + this.job.revision : '' );
		link.classList.remove( 'disabled' );
		this._updateHandles();
		this.info( 'Morph ready: ' + this.morph.faceCount + ' merged triangles in ' + this.morph.patches.size + ' patches.' );

	}

	/** Feature ends in the morph view: A positions from mesh A, B positions from mesh B. */
	_updateHandles() {

		const sa = this.viewA.surface, sb = this.viewB.surface;
		if ( ! sa || ! sb ) return;
		const features = this.decomposition ? this.decomposition.features : this.net.features;
		const list = [];
		features.forEach( ( f, i ) => {

			if ( ! Number.isInteger( f.a ) || ! Number.isInteger( f.b ) ) return;
			const t = this.net.trajectories.get( i ) || {};
			list.push( { feature: i, a: sa.position( f.a ).toArray(), b: sb.position( f.b ).toArray(), tangent_a: t.tangent_a, tangent_b: t.tangent_b } );

		} );
		this.handles.setFeatures( list );
		this.handles.visible = $( 'show-handles' ).checked;

	}

	async onTangentsChanged( feature, t ) {

		try {

			this.net.setTrajectory( feature, { tangent_a: t.tangent_a, tangent_b: t.tangent_b } );
			await this.pushTrajectories();

		} catch ( e ) {

			this.error( e );

		}

	}

	/** PUT the trajectories; then fetch the new revision's frames and swap them in. */
	async pushTrajectories() {

		if ( ! this.job || this.job.state !== 'done' ) return null;
		const body = { trajectories: this.net.toJSON().trajectories || [], options: { easing: $( 'easing' ).value } };
		const started = performance.now();
		const job = await this.api.putTrajectories( this.job.id, body );
		this.job = job;
		// A follow stream brings the new revision's frames itself (the server sends them before it
		// answers the PUT, on another connection, so they may still be on their way); otherwise,
		// or when they do not come, fetch the revision's result.drc.
		this.trajectoryFramesFrom = 'stream';
		if ( ! await this._streamRevision( job.id, job.revision, 5000 ) ) {

			this.trajectoryFramesFrom = 'result.drc';
			const frames = new StreamFrameParser().parseAll( await this.api.getResultDrc( job.id, job.revision ) );
			await Promise.all( frames.map( ( f ) => this._addFrame( f ) ) );

		}

		await this._pendingFrames;
		const link = $( 'download-glb' );
		link.href = this.api.resultGlbUrl( job.id ) + '?revision=' + job.revision;
		this.lastTrajectoryUpdateMs = performance.now() - started;
		this.info( 'Trajectories updated (revision ' + job.revision + ', ' + this.lastTrajectoryUpdateMs.toFixed( 0 ) + ' ms round trip).' );
		return job;

	}

	/**
	 * Resolves true once the open follow stream of job `jobId` has announced revision `revision`
	 * (its frames are then queued in _addFrame), false when there is no such stream or it does
	 * not come within `ms`.
	 */
	_streamRevision( jobId, revision, ms ) {

		const stream = this.stream;
		if ( ! stream || ! stream.followed || stream.jobId !== jobId ) return Promise.resolve( false );
		if ( stream.revision !== null && stream.revision >= revision ) return Promise.resolve( true );
		return new Promise( ( resolve ) => {

			const timer = setTimeout( () => done( false ), ms );
			const done = ( ok ) => {

				clearTimeout( timer );
				this._revisionWaiters = ( this._revisionWaiters || [] ).filter( ( w ) => w !== waiter );
				resolve( ok );

			};

			const waiter = { revision, done };
			this._revisionWaiters = ( this._revisionWaiters || [] ).concat( [ waiter ] );

		} );

	}

	/** Saves result.glb of the current revision as morph.glb. */
	async downloadResult() {

		if ( ! this.job || this.job.state !== 'done' ) throw new Error( 'No finished job to download.' );
		const bytes = await this.api.getResultGlb( this.job.id, this.job.revision || undefined );
		const a = document.createElement( 'a' );
		a.href = URL.createObjectURL( new Blob( [ bytes ], { type: 'model/gltf-binary' } ) );
		a.download = 'morph-' + this.job.id.slice( 0, 8 ) + ( this.job.revision ? '-r' + this.job.revision : '' ) + '.glb';
		document.body.appendChild( a );
		a.click();
		a.remove();
		setTimeout( () => URL.revokeObjectURL( a.href ), 5000 );
		return bytes.byteLength;

	}

	setEasing( text ) {

		this.morph.setEasing( parseEasing( text ) );
		this.viewMorph.requestRender();
		return this;

	}

	setTime( t ) {

		this.playback.seek( t );
		return this;

	}

	// ---- messages -------------------------------------------------------------------------

	/** Shows a note; returns its element (to update or remove it). */
	info( text ) {

		return this._message( text, 'info' );

	}

	warn( text ) {

		return this._message( text, 'warn' );

	}

	/** Shows an error; highlights the feature or patch it names. */
	error( e ) {

		const text = e instanceof ApiError ? e.message + ( e.code ? '  [' + e.code + ( e.status ? ', HTTP ' + e.status : '' ) + ']' : '' ) : ( e && e.message ) || String( e );
		this._message( text, 'error' );
		const named = namedElements( e );
		if ( named.feature >= 0 || named.patch >= 0 ) {

			this.highlight = named;
			this.redrawNet();

		}

		console.warn( 'polymorph:', text );

	}

	_message( text, kind ) {

		const el = document.createElement( 'div' );
		el.className = 'msg ' + kind;
		el.textContent = text;
		const box = $( 'messages' );
		box.prepend( el );
		while ( box.children.length > 6 ) box.lastChild.remove();
		return el;

	}

	_clearMessages() {

		$( 'messages' ).textContent = '';

	}

	// ---- internals ------------------------------------------------------------------------

	_ready() {

		if ( ! this.mesh.a || ! this.mesh.b ) {

			this.error( new Error( 'Choose or upload both meshes first.' ) );
			return false;

		}

		if ( this.net.features.length === 0 ) {

			this.error( new Error( 'Pick at least one feature pair (click a vertex on A, then on B).' ) );
			return false;

		}

		return true;

	}

	_chainAt( side, vertexId ) {

		// The chain whose preview path passes nearest to the vertex (for remove/split tools).
		const surface = this.views[ side ].surface;
		const p = surface.position( vertexId );
		let best = null, bestD = Infinity;
		for ( const e of this.net.edges() ) {

			const path = this._cachedPath( side, e.from, e.to );
			if ( ! path ) continue;
			path.points.forEach( ( q, k ) => {

				const d = p.distanceToSquared( new Vector3().fromArray( q ) );
				if ( d < bestD ) {

					bestD = d;
					best = { from: e.from, to: e.to, index: k, path, otherPath: this._cachedPath( side === 'a' ? 'b' : 'a', e.from, e.to ) };

				}

			} );

		}

		if ( ! best || Math.sqrt( bestD ) > this.views[ side ].radius * 0.08 ) return null;
		return best;

	}

	_pathKey( side, i, j ) {

		const f = this.net.features;
		return f[ i ][ side ] + '-' + f[ j ][ side ];

	}

	_cachedPath( side, i, j ) {

		const entry = this.pathCache[ side ].get( this._pathKey( side, i, j ) );
		return entry && entry.value ? entry.value : null;

	}

	_drawPreview( side, i, j ) {

		const f = this.net.features;
		if ( ! f[ i ] || ! f[ j ] ) return;
		const from = f[ i ][ side ], to = f[ j ][ side ];
		if ( ! Number.isInteger( from ) || ! Number.isInteger( to ) ) return;
		const key = from + '-' + to;
		let entry = this.pathCache[ side ].get( key );
		if ( ! entry ) {

			entry = { value: null, promise: null };
			entry.promise = this.api.path( this.mesh[ side ].id, from, to ).then( ( p ) => {

				entry.value = p;
				this.redrawNet();

			} ).catch( ( e ) => {

				this.pathCache[ side ].delete( key );
				this.error( e );

			} );
			this.pathCache[ side ].set( key, entry );

		}

		if ( entry.value ) this.views[ side ].addPolyline( entry.value.points, { color: 0xff8844, ids: entry.value.vertices } );

	}

	/** Patch of every displayed face of one side, from the decomposition's chains (cached). */
	_facePatches( side ) {

		const d = this.decomposition;
		d._painted = d._painted || {};
		if ( ! d._painted[ side ] ) {

			const s = this.views[ side ].surface;
			const out = paintPatches( s.cornerIds, s.positions, d, side, { locateFace: ( p ) => s.locateFace( p ) } );
			if ( out.unmatched.length ) this.warn( 'Mesh ' + side.toUpperCase() + ': could not place patch' + ( out.unmatched.length > 1 ? 'es ' : ' ' ) + out.unmatched.join( ', ' ) + ' on the display mesh.' );
			d._painted[ side ] = out.facePatch;

		}

		return d._painted[ side ];

	}

	/** Resolves when every requested chain preview has arrived. */
	async previewsSettled() {

		for ( ; ; ) {

			const pending = [ ...this.pathCache.a.values(), ...this.pathCache.b.values() ].filter( ( e ) => ! e.value );
			if ( ! pending.length ) return;
			await Promise.all( pending.map( ( e ) => e.promise ) );

		}

	}

	_renderFeatureList() {

		const list = $( 'feature-list' );
		list.textContent = '';
		this.net.features.forEach( ( f, i ) => {

			const li = document.createElement( 'li' );
			li.value = i;
			const chains = this.net.edges().filter( ( e ) => e.from === i || e.to === i ).length;
			li.textContent = 'A ' + JSON.stringify( f.a ) + ' ↔ B ' + JSON.stringify( f.b ) + ( chains ? ' · ' + chains + ' chain' + ( chains > 1 ? 's' : '' ) : '' );
			if ( this.session.selected === i ) li.className = 'selected';
			if ( this.highlight.feature === i ) li.className = 'highlight';
			list.appendChild( li );

		} );

	}

	_setProgress( fraction, label ) {

		$( 'progress-bar' ).style.width = ( 100 * Math.max( 0, Math.min( 1, fraction ) ) ).toFixed( 1 ) + '%';
		$( 'progress-label' ).textContent = label;

	}

	_setPlaybackEnabled( on ) {

		$( 'play' ).disabled = ! on;
		$( 'timeline' ).disabled = ! on;
		if ( ! on ) $( 'download-glb' ).classList.add( 'disabled' );

	}

	_showTime( t ) {

		this.morph.setTime( t );
		$( 'timeline' ).value = String( t );
		$( 'time-label' ).textContent = 't = ' + t.toFixed( 2 );
		this.viewMorph.requestRender();

	}

	_loop( now ) {

		const dt = Math.min( 0.1, ( now - this._lastFrameTime ) / 1000 );
		this._lastFrameTime = now;
		this.playback.tick( dt );
		// Touch the DOM only on a change: rewriting text every frame repaints the page every frame.
		const label = this.playback.playing ? 'Pause' : 'Play';
		if ( this._playLabel !== label ) $( 'play' ).textContent = this._playLabel = label;
		this.viewA.render();
		this.viewB.render();
		this.viewMorph.render();
		requestAnimationFrame( ( t ) => this._loop( t ) );

	}

	_bindUi() {

		const guard = ( fn ) => ( ...args ) => Promise.resolve().then( () => fn( ...args ) ).catch( ( e ) => this.error( e ) );
		for ( const side of [ 'a', 'b' ] ) {

			$( 'mesh-' + side ).addEventListener( 'change', guard( ( e ) => this.selectMesh( side, e.target.value ) ) );
			$( 'upload-' + side ).addEventListener( 'change', guard( async ( e ) => {

				const file = e.target.files[ 0 ];
				e.target.value = '';
				if ( file ) await this.upload( side, file );

			} ) );

		}

		$( 'link-cameras' ).addEventListener( 'change', ( e ) => this.setLinkCameras( e.target.checked ) );
		for ( const r of document.querySelectorAll( 'input[name="mode"]' ) ) r.addEventListener( 'change', () => this.setMode( r.value ) );
		for ( const r of document.querySelectorAll( 'input[name="tool"]' ) ) r.addEventListener( 'change', () => this.setTool( r.value ) );
		$( 'finish' ).addEventListener( 'click', () => this.finishChain() );
		$( 'clear-net' ).addEventListener( 'click', () => this.clearNet() );
		$( 'decompose' ).addEventListener( 'click', guard( () => this.decompose() ) );
		$( 'save-features' ).addEventListener( 'click', () => this.saveFeatures() );
		$( 'load-features' ).addEventListener( 'change', guard( async ( e ) => {

			const file = e.target.files[ 0 ];
			e.target.value = '';
			if ( file ) this.loadFeatures( await file.text() );

		} ) );
		$( 'run-job' ).addEventListener( 'click', guard( () => this.runJob() ) );
		$( 'download-glb' ).addEventListener( 'click', ( e ) => {

			// Fetch through the API client (it carries the bearer token), then save as a file.
			e.preventDefault();
			this.downloadResult().catch( ( err ) => this.error( err ) );

		} );
		$( 'cancel-job' ).addEventListener( 'click', guard( () => this.cancelJob() ) );
		$( 'play' ).addEventListener( 'click', () => this.playback.toggle() );
		$( 'timeline' ).addEventListener( 'input', ( e ) => this.playback.seek( parseFloat( e.target.value ) ) );
		$( 'speed' ).addEventListener( 'change', ( e ) => this.playback.setSpeed( parseFloat( e.target.value ) ) );
		$( 'repeat' ).addEventListener( 'change', ( e ) => this.playback.setRepeat( e.target.value ) );
		$( 'easing' ).addEventListener( 'change', ( e ) => this.setEasing( e.target.value ) );
		$( 'show-handles' ).addEventListener( 'change', ( e ) => {

			this.handles.visible = e.target.checked;
			this.viewMorph.requestRender();

		} );
		window.addEventListener( 'keydown', ( e ) => {

			if ( e.target.tagName === 'INPUT' && e.target.type !== 'range' ) return;
			if ( e.key === ' ' && ! $( 'play' ).disabled ) {

				e.preventDefault();
				this.playback.toggle();

			} else if ( e.key === 'Enter' ) this.finishChain();
			else if ( e.key === 'Escape' ) {

				this.session.cancelPending();
				this.redrawNet();

			}

		} );

	}

}

