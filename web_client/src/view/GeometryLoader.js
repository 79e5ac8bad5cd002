// Loads /meshes/{id}/geometry (a Draco-compressed glb with POSITION and _VERTEX_ID) into a
// SurfaceMesh. The Draco part decodes in DracoWorkerDecoder's workers.

import { Loader } from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { SurfaceMesh } from './SurfaceMesh.js';

const PREFIX = 'GeometryLoader: ';

export class GeometryLoader extends Loader {

	constructor( manager ) {

		super( manager );
		this.gltfLoader = new GLTFLoader( manager );
		this.dracoDecoder = null;

	}

	setDracoDecoder( decoder ) {

		this.dracoDecoder = decoder;
		this.gltfLoader.setDRACOLoader( decoder );
		return this;

	}

	/** Parses glb bytes; resolves to a SurfaceMesh. */
	parseAsync( buffer ) {

		return new Promise( ( resolve, reject ) => {

			this.gltfLoader.parse( buffer, '', ( gltf ) => {

				let geometry = null;
				gltf.scene.traverse( ( o ) => {

					if ( ! geometry && o.isMesh ) geometry = o.geometry;

				} );
				if ( ! geometry ) {

					reject( new Error( PREFIX + 'the glb has no triangle mesh' ) );
					return;

				}

				try {

					resolve( new SurfaceMesh( geometry ) );

				} catch ( e ) {

					reject( e );

				}

			}, ( e ) => reject( new Error( PREFIX + ( e && e.message ? e.message : String( e ) ) ) ) );

		} );

	}

	load( url, onLoad, onProgress, onError ) {

		fetch( url ).then( ( r ) => {

			if ( ! r.ok ) throw new Error( PREFIX + url + ': HTTP ' + r.status );
			return r.arrayBuffer();

		} ).then( ( b ) => this.parseAsync( b ) ).then( onLoad ).catch( onError );

	}

	loadAsync( url ) {

		return new Promise( ( resolve, reject ) => this.load( url, resolve, undefined, reject ) );

	}

	dispose() {

		if ( this.dracoDecoder ) this.dracoDecoder.dispose();

	}

}
